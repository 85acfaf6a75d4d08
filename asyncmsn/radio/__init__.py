"""The radio: broadcast channel, range index, loss and delay models."""
