"""Control laws: the virtual-spring deployment law of the paper."""
