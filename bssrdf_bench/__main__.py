import sys

from bssrdf_bench.cli import main

sys.exit(main())
