"""Behaviour: the goal autoencoder and the three-level policy (selector -> manager -> worker),
all instances of one imagined actor-critic, trained on imagined rollouts of the world model."""
