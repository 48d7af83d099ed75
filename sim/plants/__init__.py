"""Plant models, one module per plant."""
