import sys

from rcmcal.cli.main import main

sys.exit(main())
