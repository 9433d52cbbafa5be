"""The JR3 wrist force/torque sensor model."""
