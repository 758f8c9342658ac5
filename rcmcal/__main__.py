import sys

from rcmcal.cli import main

sys.exit(main())
