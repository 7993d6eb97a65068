"""The operating point: sun speed and the input/output torque pair.

By default the output torque balances the input exactly, T_L = T_D i_sc^r (Eq. (1)), so the
train's rigid-body mode (the Willis kinematics, a zero-stiffness mode of the torsional model) does
not accelerate.  An unbalanced pair is accepted only when asked for; the train then speeds up or
slows down and the deviations from nominal rotation grow without bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from epicycle.errors import ConfigError, check_range
from epicycle.model.train import GearTrain

__all__ = ["OperatingPoint", "parse_torque"]


@dataclass(frozen=True)
class OperatingPoint:
    """Sun speed [r/min], input torque T_D [N m] on the sun, load torque T_L [N m] on the carrier.

    Use :meth:`balanced` to build the usual point with T_L = T_D i.
    """

    sun_speed_rpm: float
    input_torque: float
    load_torque: float
    rated_torque: float | None = None

    def __post_init__(self):
        check_range("operating.sun_speed_rpm", self.sun_speed_rpm, 0, 1e6, lo_open=True, unit="r/min")
        check_range("operating.input_torque_Nm", self.input_torque, 0, 1e8, unit="N m")
        check_range("operating.load_torque_Nm", self.load_torque, 0, 1e9, unit="N m")

    @classmethod
    def balanced(cls, train: GearTrain, sun_speed_rpm, input_torque, rated_torque=None):
        """Operating point with T_L = T_D (z_s + z_r) / z_s."""
        t_d = check_range("operating.input_torque_Nm", input_torque, 0, 1e8, unit="N m")
        return cls(float(sun_speed_rpm), t_d, t_d * train.ratio_sun_carrier, rated_torque)

    def is_balanced(self, train: GearTrain) -> bool:
        return math.isclose(self.load_torque, self.input_torque * train.ratio_sun_carrier, rel_tol=1e-12, abs_tol=1e-12)

    @property
    def sun_speed(self) -> float:
        """Sun speed [rad/s]."""
        return self.sun_speed_rpm * 2 * math.pi / 60

    @property
    def torque_percent(self) -> float | None:
        """Input torque as % of the rated torque, or None without a rated torque."""
        return None if not self.rated_torque else 100 * self.input_torque / self.rated_torque


def parse_torque(text, rated_torque, field="operating.input_torque"):
    """Parse a torque with its unit: ``"50%"`` (of ``rated_torque``) or ``"345.5Nm"`` (also
    ``"345.5 N m"``, ``"345.5N·m"``) into N m.  A bare number is refused: its unit would be a guess.
    """
    s = str(text).strip()
    forms = "'50%' (of the rated torque) or '345.5Nm'"
    if s.endswith("%"):
        pct = check_range(f"{field}_percent", s[:-1].strip(), 0, 1000, unit="%")
        if not rated_torque:
            raise ConfigError(f"{field}_percent = {s!r}: a percentage needs operating.rated_torque_Nm in the configuration")
        return pct / 100 * rated_torque
    compact = s.replace(" ", "").replace("\u00b7", "").replace("*", "")
    for unit in ("nm", "n.m"):
        if compact.lower().endswith(unit) and compact[:-len(unit)]:
            return check_range(f"{field}_Nm", compact[:-len(unit)], 0, 1e8, unit="N m")
    try:
        float(s)
    except ValueError:
        raise ConfigError(f"{field} = {s!r}: not a torque (accepted: {forms})") from None
    raise ConfigError(f"{field} = {s!r}: give the unit (accepted: {forms})")
