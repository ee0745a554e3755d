"""FMI 2.0 export: :func:`export_fmu` (``python -m lagrange_gen fmu MODEL.py [--out FILE.fmu]``).

- :mod:`.description`: the FMU's variables (parameters, inputs and their companion rates
  ``u_dot``/``u_ddot``, states ``x = [q, q'_f]``, derivatives, outputs) and ``modelDescription.xml``;
- :mod:`.export`: the archive (C sources, the binary of this platform), cached by content hash;
- the ``fmu`` command is :mod:`lagrange_gen.cli.fmu`.

See ``docs/fmu.md``.
"""
from __future__ import annotations

from lagrange_gen.fmu.description import FmuInterface, interface, model_description, needed_rates
from lagrange_gen.fmu.export import FMU_EXTRA, constraint_checks, export_fmu, fmi_headers, friction_contacts

__all__ = ["export_fmu", "interface", "model_description", "needed_rates", "FmuInterface", "fmi_headers",
           "constraint_checks", "friction_contacts", "FMU_EXTRA"]
