"""python3 -m verification {report,regress,convergence,bench,stability,reference,exact}"""
import sys

from verification.cli import main

sys.exit(main())
