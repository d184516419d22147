"""
The map between a driver's joint angles and the model's: per-joint offset and sign.

A real arm's driver need not use the model's (Armstrong's) zero and direction for each joint.
One convention, used by the bag reader, ``analyze``, ``replay`` and the controller node's
``joint_offsets`` / ``joint_signs`` parameters (which apply it inline per state)::

    q_model   = sign * (q_driver - offset)        # positions, rad
    qd_model  = sign * qd_driver                  # velocities (the offset is constant)
    tau_model = sign * tau_driver                 # torques, both ways:
    tau_driver = sign * tau_model                 # sign is +1 or -1, its own inverse

``offset`` is the driver's reading when the model's angle is zero; ``sign`` is -1 where the
driver counts the joint the other way. The defaults (0, +1) are the identity. No numba or
rclpy here: the controller node can apply it per state at no cost.
"""

from dataclasses import dataclass

import numpy as np

from puma_fuzzy_ctc.errors import ConfigError

__all__ = ['JointMap']


@dataclass(frozen=True)
class JointMap:
    """
    Per-joint offsets (rad) and signs (+1 or -1) from driver angles to model angles.

    Attributes
    ----------
    offsets : tuple of float
        The driver's angle at the model's zero, per joint.
    signs : tuple of float
        +1 (same direction) or -1 (opposite), per joint.

    """

    offsets: tuple = (0.0, 0.0, 0.0)
    signs: tuple = (1.0, 1.0, 1.0)

    def __post_init__(self):
        offsets = tuple(float(v) for v in self.offsets)
        signs = tuple(float(v) for v in self.signs)
        if len(offsets) != len(signs):
            raise ConfigError(f'joint offsets {list(offsets)} and signs {list(signs)} differ '
                              'in length; give one of each per joint')
        if not all(np.isfinite(offsets)):
            raise ConfigError(f'joint offsets must be finite numbers (rad); got {list(offsets)}')
        if any(s not in (1.0, -1.0) for s in signs):
            raise ConfigError(f'joint signs must be +1 or -1; got {list(signs)}')
        object.__setattr__(self, 'offsets', offsets)
        object.__setattr__(self, 'signs', signs)

    @property
    def is_identity(self):
        """Whether every offset is 0 and every sign +1."""
        return all(o == 0.0 for o in self.offsets) and all(s == 1.0 for s in self.signs)

    def positions(self, q_driver):
        """Map driver positions to the model's (last axis: the joints)."""
        return np.asarray(self.signs) * (np.asarray(q_driver, dtype=float)
                                         - np.asarray(self.offsets))

    def velocities(self, qd_driver):
        """Map the driver's velocities to the model's; accelerations alike."""
        return np.asarray(self.signs) * np.asarray(qd_driver, dtype=float)

    def torques_to_model(self, tau_driver):
        """Return model torques for torques measured or commanded in driver coordinates."""
        return np.asarray(self.signs) * np.asarray(tau_driver, dtype=float)

    def as_dict(self):
        """Plain dict (for JSON and a bag's parameters record)."""
        return {'joint_offsets': list(self.offsets), 'joint_signs': list(self.signs)}
