"""``python -m lagrange_gen``: see :mod:`lagrange_gen.cli.main`."""
import sys

from lagrange_gen.cli.main import main

sys.exit(main())
