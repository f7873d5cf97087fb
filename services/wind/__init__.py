"""The wind field service: `wakefield serve wind`."""
