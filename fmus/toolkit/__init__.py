"""The generic build toolkit: turns a recipe into an FMU.

pythonfmu FMUs (pythonfmu_build, with every pythonfmu workaround in pythonfmu_compat,
the runtime staged into each FMU, the loader shim in pythonfmu_shim/), native C FMUs
(native_build over the C core in native/, their model descriptions in
native_description), system FMUs in fmpy's container (system_fmu), and what they all
share: the one ModelStructure writer (model_structure), units, reference sets, the
held inputs of a Model Exchange run (model_exchange).  It imports no model folder, no
control law and nothing of the application.
"""

__all__: list[str] = []
