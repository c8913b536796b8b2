"""Physical constants, stated once (SI units)."""

GRAVITY = 9.81  # m/s^2, downwards (-Y in the canonical frame)
