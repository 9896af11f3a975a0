"""``python -m pus6.codegen``: see :mod:`pus6.codegen.writer`."""

from .writer import main

raise SystemExit(main())
