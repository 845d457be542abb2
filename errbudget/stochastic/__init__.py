"""Error sources as shaping filters, exact discretisation and the one propagation engine."""
