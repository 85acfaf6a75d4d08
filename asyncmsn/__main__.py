"""Allow ``python -m asyncmsn``."""

from asyncmsn.cli import main

raise SystemExit(main())
