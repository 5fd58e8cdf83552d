"""Scharstein-Briggs self-similar landmarks: generator, detector, bar code, self-localisation."""
