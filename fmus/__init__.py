"""The project's FMUs: one folder per FMU (recipe, slave script or C model, readme,
reference sets), the build toolkit that makes them (``fmus.toolkit``) and the list of
them that ``tora-cosim build`` builds (``fmus.build``)."""

__all__ = ["build"]
