"""The lockstep simulation: vehicle core + link core + station cores, no sockets, no sleeps."""
