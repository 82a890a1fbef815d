"""The truth a method is measured against: the exact half-space solutions and the stored references (building them, their file)."""
