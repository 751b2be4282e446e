"""Training: glue between the brachiation task and rsl-rl's OnPolicyRunner."""
