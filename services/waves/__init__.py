"""The waves field service: `wakefield serve waves`."""
