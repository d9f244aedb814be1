"""``python -m ccm_opt.cli``: the same as the ``ccm-opt`` command."""

from .command import main

raise SystemExit(main())
