"""Synthetic worlds with exact ground truth. Import the submodule you need (room, paths, chessboard, ...)."""
