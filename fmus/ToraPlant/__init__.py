"""ToraPlant.fmu's folder: recipe.py (what goes into the FMU), README.md, references/."""
