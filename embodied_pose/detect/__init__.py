"""2D person detection on video frames (mediapipe BlazePose), person tracking and the detection cache."""
