"""torchrr: response reconstruction for durability testing, in PyTorch."""

__version__ = "0.1.0"
