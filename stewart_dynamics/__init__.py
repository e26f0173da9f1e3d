"""
Stewart_dynamics: inverse dynamic model of a Gough-Stewart platform (6 UPS legs) for ROS 2.

After G. Fried, K. Djouani, D. Borojeni, S. Iqbal, "An Inverse Dynamic Model of the Gough-Stewart
Platform". The core (this package's top level, :mod:`.parameters`, :mod:`.kinematics`,
:mod:`.dynamics`,
:mod:`.model`) is pure NumPy and imports no ROS module::

    from stewart_dynamics import PlatformModel
    model = PlatformModel.from_yaml("config/stewart_platform.yaml", "stewart_feedforward")
    r = model.inverse_dynamics(position, orientation, linear_velocity, angular_velocity,
                               linear_acceleration, angular_acceleration)
    r.lengths, r.rates, r.accelerations, r.forces   # (N, 6), legs 1..6
"""

from stewart_dynamics.model.model import InverseDynamicsResult, PlatformModel
from stewart_dynamics.model.parameters import ParameterError, PlatformParameters

__all__ = ['PlatformModel', 'PlatformParameters', 'InverseDynamicsResult', 'ParameterError']
__version__ = '0.1.0'
