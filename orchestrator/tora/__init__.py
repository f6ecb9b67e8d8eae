"""The application on top of the generic co-simulation core: the TORA closed loop of
the paper (its default system and constants), the experiment (reproduce, metrics,
figures, references), sweeps on Dask and the ``tora-cosim`` command line."""

__all__: list[str] = []
