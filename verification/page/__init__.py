"""The report's page: its collection of runs, its sections, figures, templates and the answer table."""
