"""Array kernels: arrays in, arrays out, float64, no ipoa types, no Pinocchio or Coal.

The bottom layer of the package: closed-form distances between segments and points,
segments, boxes and cylinders (:mod:`.distances`), rotations from axes (:mod:`.rotations`),
capsule fits to points (:mod:`.fitting`), the joints' sines and cosines (:mod:`.trig`), and
the numba kernels (:mod:`.compiled`, :mod:`.convex`, :mod:`.exact_terms`, :mod:`.cmaes`).
"""
