"""The IRICo DMU trailer car (seed 000) with S1002/UIC60 wheel-rail contact tables instead of the conicity law.

Runs ``dmu_trailer.py`` with ``WHEEL_RAIL = "profiles"``: each wheel's rolling radius and contact
angle from the rigid contact tables of the S1002 wheel on the UIC60 1:40 rail (gauge 1435 mm,
flange back 1360 mm, r0 = 430 mm), Polach's creep at the normal load ``Q / cos(delta)``, the
normal contact (vertical load, roll moment and the lateral part of the normal force: the
gravitational stiffness and the flange force) from one potential, the rigid contact's approach
``ProfileContact.approach`` (axle rise and roll of the table), instead of the flange clearance
spring.  Outputs ``YQ1l``, ``YQ1r`` (the leading wheelset's derailment quotients).
docs/wheel_rail.md, section 6 (and there, why the rolling-radius change used as the wheel's rise
made an earlier version of this model diverge laterally from 36 km/h).
"""
import runpy
from pathlib import Path

_ns = runpy.run_path(str(Path(__file__).with_name("dmu_trailer.py")), init_globals={"WHEEL_RAIL": "profiles"})
model = _ns["model"]
WHEEL_POSITIONS = _ns["WHEEL_POSITIONS"]
