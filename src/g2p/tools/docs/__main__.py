"""``python -m g2p.tools.docs``: the same as ``g2p docs``."""

import sys

from g2p.tools.docs.command import main

sys.exit(main())
