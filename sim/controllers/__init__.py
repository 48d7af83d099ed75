"""Controllers, one module per controller family, each citing its paper's equations."""
