import sys

from eecl_lite.cli import main

sys.exit(main())
