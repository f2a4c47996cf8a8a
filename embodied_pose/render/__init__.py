"""Pictures of a result: keypoint/body overlays, MuJoCo scene renders, plots and the HTML report."""
