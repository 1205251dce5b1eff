# @package _global_
# The project's settings (the default): what the configs of every group say, nothing changed.

preset: learn
