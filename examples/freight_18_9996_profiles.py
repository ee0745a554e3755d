"""The Malik et al. gondola car with S1002/UIC60 wheel-rail contact tables instead of the conicity law.

Runs ``freight_18_9996.py`` with ``WHEEL_RAIL = "profiles"``: each wheel's rolling radius and
contact angle come from the rigid contact tables of the S1002 wheel on the UIC60 1:40 rail
(gauge 1435 mm, flange back 1360 mm, r0 = 475 mm, +-25 mm; ``lagrange_gen.track.ContactGeometry``),
the creep forces from Kalker's linear law with the paper's F_0 saturated at mu N = 0.3 N by
Shen-Hedrick-Elkins' factor (``CREEP = "saturated"``, the default; the factor taken at the wheel's
own creepage and elastic load, so the massless rails' equations stay linear in their rates;
``CREEP = "kalker"``: unsaturated), the lateral part of the normal force from the contact
angle: the gravitational stiffness and the flange force (no flange spring), both with the track's
vertical deflection under each wheel from one potential that holds the static wheel load
(``NORMAL = "static"``, the default; ``"unilateral"``: lift-off; ``"incremental"``: the model
before session 8, without it), the rigid contact's approach
(``ProfileContact.approach``: the table's axle rise and roll at the wheelset centre's
displacement, so the contact's stiffness is symmetric); each contact jump a +-5 um load-transfer
band (``TRANSFER``, ``LOCATED`` in freight_18_9996.py).  Outputs ``YQ_111``, ``YQ_112``
(derailment quotients of the leading wheelset) and ``Yn_111``, ``Yn_112`` (lateral normal
forces).  docs/wheel_rail.md.
"""
import runpy
from pathlib import Path

_ns = runpy.run_path(str(Path(__file__).with_name("freight_18_9996.py")), init_globals={"WHEEL_RAIL": "profiles"})
model = _ns["model"]
