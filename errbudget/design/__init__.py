"""Design decisions: the cheapest choice of parts that meets the spec, and the sensitivities of the error."""
