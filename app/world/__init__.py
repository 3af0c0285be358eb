"""The true world: scenes, camera configurations and rigs, targets."""
