"""ccm_opt: the collision cone method of reactive obstacle avoidance."""
