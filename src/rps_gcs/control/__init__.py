"""Station controllers: SPASM (eq. 29 with projection (39)-(40)) and the LQR baseline."""
