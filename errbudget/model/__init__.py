"""The model file: its schema, loading, parameter keys and requirements."""
