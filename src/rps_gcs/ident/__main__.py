import sys

from rps_gcs.ident.cli import main

sys.exit(main())
