"""Running a MuJoCo scene: the step loop with the muscle callbacks, the settled operating
point and its one-step linearisation, the 1-DOF device of the virtual-wall experiment, and the
dm_control environment of the coupled scene, with a servo controller as its policy."""
