"""Running a MuJoCo scene: the step loop with the muscle callbacks, the settled operating
point and its one-step linearisation, and the dm_control environment of the coupled scene."""
