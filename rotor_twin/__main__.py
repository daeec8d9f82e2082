"""``python -m rotor_twin ...`` is the rotor-twin command."""
from .entry import cli

if __name__ == "__main__":
    cli()
