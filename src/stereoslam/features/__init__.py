"""Corner detectors (Prewitt-AND, Harris-Stephens, Shi-Tomasi), non-maximum suppression, census descriptors."""
