"""The water field service: `wakefield serve water`."""
