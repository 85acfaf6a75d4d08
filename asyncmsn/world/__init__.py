"""The environment robots deploy in: an arena, solid obstacles, and the walls they make.

``asyncmsn.world.world.World`` is built from the ``world`` config section; ``impact``
finds when a robot's closed-form motion first meets a wall; ``shapes`` holds the plane
geometry. Kept import-light so that validating a config does not compile kernels.
"""
