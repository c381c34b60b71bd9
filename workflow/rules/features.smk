# stage: features (being built)
