"""The paper's experiments as library functions: arrays in, a result object out (plots live in ``rig``).

* :func:`static_characteristic` - peak damper torque against frequency for a forced sine angle (Fig. 1)
* :func:`resonance_sweep` - steady-state peak angle against frequency ratio per current (Fig. 3)
* :func:`drop_test` - arm pressed to 5 deg and released, 0 A and 1 A, Bouc-Wen and Dahl (Fig. 22)
* :func:`hysteresis_loops` - damper torque against angle and velocity, 0 A and 1 A (Figs. 23, 24)
"""

from models.experiments.drop import DropResult, drop_test
from models.experiments.loops import LoopsResult, hysteresis_loops
from models.experiments.resonance import ResonanceResult, resonance_sweep
from models.experiments.static import StaticResult, static_characteristic

EXPERIMENTS = {
    "static": static_characteristic,
    "resonance": resonance_sweep,
    "drop": drop_test,
    "loops": hysteresis_loops,
}

__all__ = [
    "EXPERIMENTS",
    "DropResult",
    "LoopsResult",
    "ResonanceResult",
    "StaticResult",
    "drop_test",
    "hysteresis_loops",
    "resonance_sweep",
    "static_characteristic",
]
