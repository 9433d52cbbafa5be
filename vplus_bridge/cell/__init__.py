"""Driving a robot cell: one controller client interface and the damping skill on top of it."""
