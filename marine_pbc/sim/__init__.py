"""The MuJoCo side of marine_pbc: model loading and the control-callback adapter.

Everything that imports ``mujoco`` lives in this subpackage; physics, control
and allocation modules are pure numpy.
"""

from marine_pbc.sim.mujoco.model import CompiledVehicle, load_vehicle
from marine_pbc.sim.mujoco.simulator import OpenLoop, Simulator, control_callback

__all__ = ["CompiledVehicle", "OpenLoop", "Simulator", "control_callback", "load_vehicle"]
