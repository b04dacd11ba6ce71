"""Human-facing output: the text summary, and (lazily) figures and reports."""
