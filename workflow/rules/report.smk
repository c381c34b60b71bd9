# stage: report (being built)
