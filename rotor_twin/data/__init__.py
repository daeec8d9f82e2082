"""Reference data shipped with rotor_twin (the paper's Table A1)."""
