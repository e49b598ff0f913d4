# The software environment of every rule, for `snakemake --use-conda` users. The supported route is
# the hashed virtualenv that `make reproduce` builds from environment.lock; this file installs the
# same pins (paths relative to this file).
channels:
  - conda-forge
dependencies:
  - python=3.11.7
  - pip
  - pip:
      - --require-hashes
      - -r ../../environment.lock
