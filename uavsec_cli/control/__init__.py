"""The alternating loop and the receding horizon (Algorithm 1). Knows nothing about files."""
