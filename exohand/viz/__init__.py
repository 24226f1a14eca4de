"""Seeing the models: the meshcat viewer and scenes (:mod:`.viewer`), figures (:mod:`.plots`)."""

from . import plots, viewer
from .viewer import *  # noqa: F403 - the package re-exports the viewer's public names

__all__ = [*viewer.__all__, "plots", "viewer"]
