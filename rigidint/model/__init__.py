"""The model: gradation, packing, interface network, specimen, and the staged pipeline."""
