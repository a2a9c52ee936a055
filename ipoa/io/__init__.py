"""Files: scenes in, results out, in the format of ``docs/scene-format.md``."""
