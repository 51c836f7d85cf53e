"""The hydraulic rig of Papers C-E: full-order, reduced and PWA models, environments, sensors."""
