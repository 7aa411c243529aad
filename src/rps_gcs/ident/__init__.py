"""rps-ident: fit the station's model to a real vehicle (an excitation it flies, or a tlog)."""
