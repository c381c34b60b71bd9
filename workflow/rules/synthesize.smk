# stage: synthesize (being built)
