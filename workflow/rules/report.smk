# Report assembly: `snakemake --report report.html` gathers every output marked report().
