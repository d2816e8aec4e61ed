# The documentation site: `bash .ci/docs` installs what it needs and builds it with
# warnings as errors (`mkdocs build --strict`). Pages are Markdown under docs/; the API
# reference is generated from the docstrings (numpy style) by mkdocstrings, which reads
# the source statically (griffe), so building never imports or compiles the kernels.
site_name: flightlog
site_description: Replay, simulate and report hand-launched quadrotor recoveries
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Guide:
      - What you can run: guide/commands.md
      - What a log shows, the verdict: guide/verdict.md
      - The throw-mode shoot-out: guide/shootout.md
      - Tuning the controller: guide/tune.md
  - How-to:
      - Open the replay in Foxglove or PlotJuggler: howto/foxglove-plotjuggler.md
      - MCAP: howto/mcap.md
      - ROS 1 bags: howto/ros1-bag.md
      - ROS 2 bags: howto/ros2-bag.md
      - CSV: howto/csv.md
      - PX4 ULog: howto/ulog.md
      - ArduPilot DataFlash and MAVLink tlog: howto/ardupilot.md
      - Notebooks: howto/notebooks.md
  - Reference:
      - The paper's equations and our readings: reference/equations.md
      - Readings of the paper, and the paper's tests: reference/readings.md
      - Layout, conventions and outputs: reference/layout.md
      - Sweep and shoot-out files: reference/sweeps.md
      - Trace as MCAP: reference/trace-mcap.md
      - Python API: reference/api.md
