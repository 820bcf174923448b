"""Scenes: one TOML file per study, run as the stages it needs, reported as one HTML file.

:mod:`~ogdenfit.pipeline.scene_reader` reads tables with units and names every mistake;
:mod:`~ogdenfit.pipeline.scene_loader` validates a scene file into a
:class:`~ogdenfit.pipeline.scene.Scene` with the stages of the registry
(:mod:`ogdenfit.pipeline.stages`, the stage protocol in :mod:`~ogdenfit.pipeline.stage`);
:mod:`~ogdenfit.pipeline.runner` runs it; :mod:`ogdenfit.report` renders the result.
"""
