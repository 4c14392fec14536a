"""``python -m torchrr.experiments CONFIG [--out DIR] [--quick]``."""

from torchrr.experiments import main

raise SystemExit(main())
