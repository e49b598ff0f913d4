# Snakemake's workflow profile for local runs: used automatically by every `snakemake` started in this
# repository (also by `make reproduce` and the tests) unless another one is named with --workflow-profile.
# All cores of this machine; nothing else, so that a plain run behaves like the README says.
cores: all
