import sys

from .explorer import main

sys.exit(main())
