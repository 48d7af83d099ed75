"""The lab server: lesson loading, the FastAPI app, live sessions and the CLI."""
