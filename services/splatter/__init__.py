"""The Gaussian half of the dual map: a splat optimised online from the RGB-D stream (GSFusion's
way), rendered on request from any pose."""
