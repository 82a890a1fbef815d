"""The verification harness: drives the three solvers through their command lines, reads their
results files (one layout, scenes_and_contract.md §4), compares and reports."""
