"""The Malik et al. gondola car with the earlier smoothed dry friction, for comparison.

Runs ``freight_18_9996.py`` with ``FRICTION = "smooth"``: the wedges' friction is
``phi_0 P_K / 4 tanh(v / v_f)`` (vertical) and ``phi_y P_K / 4 tanh(v / v_f)`` (lateral), folded into
the spring elements ``cz_ij`` and ``cy_ij``, and the centre plate's yaw friction moment
``(F_cpsi + F_sb) tanh(v / w_f)`` into ``cpsi_i`` (smoothing velocities ``v_f`` = 0.01 m/s and
``w_f`` = 0.01 rad/s).  ``freight_18_9996.py`` itself defaults to true dry friction
(``components.DryFriction``); ``LAGRANGE_GEN_FREIGHT_FRICTION=smooth`` selects this variant too.
docs/studies/freight_18_9996.md, "True dry friction".
"""
import runpy
from pathlib import Path

_ns = runpy.run_path(str(Path(__file__).with_name("freight_18_9996.py")), init_globals={"FRICTION": "smooth"})
model = _ns["model"]
