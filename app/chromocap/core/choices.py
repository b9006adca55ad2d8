"""The names of the choices the command line and the window offer, where the rest can import them
and the command line can read its arguments before the pipeline loads (`chromocap process` sets
the videos decoding first, and everything else loads meanwhile)."""

LABELLINGS = ("tracking", "paper")
"""How joints are named: followed in 3D across views and time, or the thesis rule per camera."""

DERIVATIONS = ("body", "paper")
"""How the thirty CSM markers are placed around the joints: along the actor's own axes, or along
the world axes as in the thesis (SPEC section 3)."""
