"""Judging layouts: comparisons, explanations, agreement with the lab's camera masks."""
