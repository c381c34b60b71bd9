# stage: aam (being built)
