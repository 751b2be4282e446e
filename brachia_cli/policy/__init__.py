"""Policies and runs on disk: loading a checkpoint, exporting a deployable model, and the
run layout (where runs are written and policies found)."""
