# The software every rule runs with (same pins as pyproject.toml). `make study` installs them
# into .venv; `snakemake --use-conda` builds this environment instead.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - mujoco==4.0.1
      - torch==2.13.0
      - snakemake==9.27.1
      - pyarrow==26.0.1
      - polars==2.2.0
      - statsmodels==0.15.0
      - seaborn==0.13.2
      - numpy==2.4.6
      - scipy==1.17.1
      - pandas==3.1.2
      - matplotlib==3.11.2
      - pyyaml==6.0.4
      - jsonschema==4.26.0
      - imageio-ffmpeg==0.8.2
      - -e ../..
