# stage: train (being built)
