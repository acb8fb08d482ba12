"""Analysis: pure metrics on arrays (no I/O), then tables and files built on them."""
