import sys

from camplace.cli import main

sys.exit(main())
