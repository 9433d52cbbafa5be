"""The emulated cell: an FE strip on a JR3-equipped RX130 under a V+ controller."""

__version__ = "0.1.0"
