"""python3 -m verification {report,regress,convergence,bench,stability}"""
import sys

from verification.cli import main

sys.exit(main())
