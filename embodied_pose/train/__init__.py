"""Training of the learned components (the ``[train]`` extra: PyTorch on CPU). Run time needs none of it."""
