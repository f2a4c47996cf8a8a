"""Video frames in (files and image folders) and mp4 out."""
