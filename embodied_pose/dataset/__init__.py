"""Motion data at scale: the motion library, augmentation, procedural rooms and synthetic training episodes."""
