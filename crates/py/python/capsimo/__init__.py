"""capsimo: the optimal fuel-saving potential of a hybrid powertrain concept.

A thin Python skin over the Rust crates: every function here calls into the
native module ``capsimo._capsimo``. Units are SI (m/s, N, N*m, rad/s, kg, s, W);
coolant temperature in degC.
"""

from capsimo._capsimo import CapsimoError, CycleError, __version__, cycles, load_cycle

__all__ = ["CapsimoError", "CycleError", "__version__", "cycles", "load_cycle"]
