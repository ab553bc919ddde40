"""Independent references: the limbs' and the seed elbow's equations integrated by scipy, and
the elbow's linear stability, sharing no machinery with the MuJoCo models they check."""
