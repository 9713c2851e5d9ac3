"""proofs_check: machine checks of every step of the thesis proofs, and the errata registry."""
