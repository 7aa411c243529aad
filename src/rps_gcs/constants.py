"""Physical constants every package shares (a leaf: it imports nothing)."""

G_MPS2 = 9.80665  # standard gravity [m/s^2]
