# stage: evaluate (being built)
