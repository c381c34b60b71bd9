# stage: landmarks (being built)
