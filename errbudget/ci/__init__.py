"""CI checks: the accuracy gate, the baseline comparison, the diff of two budgets."""
