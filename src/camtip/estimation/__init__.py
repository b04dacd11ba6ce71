"""Pure estimation math on numpy arrays: no file is read here."""
