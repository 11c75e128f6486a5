"""Bag recording, command publishing and analysis tools of the ebooster graph."""
