"""``python -m g2p.video``: render one recorded trial (see ``g2p.video.main``), through the
command line's edge (a bad config is one line)."""

import sys

from g2p.cli import main

sys.exit(main(["video", *sys.argv[1:]]))
