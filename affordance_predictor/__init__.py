"""affordance_predictor: anticipating where a person will grasp and place objects, and how
their whole body will move to do it."""

import os as _os

# MKL's products may differ in the last bit with the memory alignment of their operands, which
# depends on each process's heap: with conditional numerical reproducibility on (the fastest
# code path for this processor, fixed), the nodes and the offline evaluation publish the same
# bits for the same input (``test_lockstep``). Read by MKL when it starts, so before any torch
# computation; a value set beforehand is kept.
_os.environ.setdefault("MKL_CBWR", "AUTO")

__version__ = "0.1.0"
