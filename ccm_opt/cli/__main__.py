"""``python -m ccm_opt.cli``: the same as the ``ccm-opt`` command."""

from .main import main

raise SystemExit(main())
