"""Function approximators with their weights passed in, never hidden inside."""
