"""``python -m dvc_pin``: the same as the ``dvc-pin`` command."""

from dvc_pin.cli import main

raise SystemExit(main())
