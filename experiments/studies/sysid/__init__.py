"""The seed's Fig 1: in-situ system identification of a splinted limb through the PHANToM."""
