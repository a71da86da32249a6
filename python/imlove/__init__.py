"""imlove: PyTorch implementation, training and ONNX export of ImLoveNet.

ImLoveNet: Chen et al., "ImLoveNet: Misaligned Image-supported Registration
Network for Low-overlap Point Cloud Pairs", SIGGRAPH 2022.
"""

__version__ = "0.1.0"
