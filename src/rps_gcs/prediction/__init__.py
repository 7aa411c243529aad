"""State prediction across the known link delay with the state transition matrix (Section III-A)."""
