# stage: stimuli (being built)
