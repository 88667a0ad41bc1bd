"""Python side of the machine simulator (the Ray driver of design studies: study_ray)."""
