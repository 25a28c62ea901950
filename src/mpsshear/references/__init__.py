"""Independent references computed on demand (a layer beside :mod:`mpsshear.analytic`: imports only
numpy, scipy and scikit-fem): :mod:`mpsshear.references.cylinder_array`, the finite-element
solution of the periodic cylinder array and its channel variant, and :mod:`mpsshear.references.startup`,
the same cell's Stokes start-up from rest in time."""
