import sys

from usd_xform.cli import main

sys.exit(main())
