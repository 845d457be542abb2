"""The error models of the report: linear plants of both mechanisations, single- and three-axis."""
