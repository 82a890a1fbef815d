"""Pure analysis: the results layout and other readers, the error measures, Richardson extrapolation, dispersion, Christoffel, wave fronts, the tiers. No solver runs here."""
