"""Gymnasium environments: a shared robot layer and one task per file."""
