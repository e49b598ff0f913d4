# The `quick` profile: the same pipeline at small sizes, for tests and a first look (minutes, not hours).
# Use with: .venv/bin/python -m snakemake --cores all --configfile config/quick.yaml
# Keys here override config/config.yaml; each stage adds its size knobs below.
stiffness:
  theta_sweep_deg: {start: 10, stop: 80, num: 71}
