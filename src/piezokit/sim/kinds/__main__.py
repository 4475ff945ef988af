"""``python -m piezokit.sim.kinds``: regenerate ``sim/_kernel.py`` from the registry."""

from piezokit.sim.kinds import REGISTRY
from piezokit.sim.kinds._codegen import kernel_path, kernel_source

if __name__ == "__main__":
    path = kernel_path()
    path.write_text(kernel_source(REGISTRY), encoding="utf-8")
    print(f"wrote {path}")
