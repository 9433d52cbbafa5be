"""vplus-bridge: active damping of oscillating deformable linear objects (DLOs).

The domain core lives in :mod:`vplus_bridge.core` (pure numpy/scipy, no I/O).
"""

__version__ = "0.1.0"
