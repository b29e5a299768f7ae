# The user manual: `make docs` builds it (strict) into site/ (git-ignored).
site_name: uav_fleet_planner
site_description: Multi-UAV data-collection missions over a wireless sensor network, on ROS 2 Jazzy
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Install: install.md
  - Architecture: architecture.md
  - Nodes:
      - planner: nodes/planner.md
      - uav_proxy: nodes/uav_proxy.md
      - coordinator: nodes/coordinator.md
      - sim_clock: nodes/sim_clock.md
      - recorder: nodes/recorder.md
      - web_view: nodes/web_view.md
  - Messages: messages.md
  - Scenarios: scenarios.md
  # Pages written on other branches; enable each line once its page is merged:
  - Launch and recording: launch.md
  - Campaigns: campaign.md
  - Message authentication: security.md
  - Reliability: reliability.md
  - MAVLink, SITL and real hosts: sitl.md
  - The algorithm: algorithm.md
  - Benchmarks: benchmarks.md
  - Troubleshooting: troubleshooting.md
