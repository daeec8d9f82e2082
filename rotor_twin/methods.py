"""The one list of shaft-model names (light to import: the CLI and the node parameters use it)."""

__all__ = ["METHODS", "METHOD_HELP"]

METHODS = ("lumped", "static", "sde", "cb", "cm")

METHOD_HELP = ("shaft model: lumped (mass), static (eigenmodes), sde (speed-dependent eigenmodes), "
               "cb (Craig-Bampton) or cm (speed-dependent complex modes; its dof counts first-order states)")
