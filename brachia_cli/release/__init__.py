"""Release: shipping a run as a policy, and measuring how fast the product runs."""
