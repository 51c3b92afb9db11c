"""`python -m report`: kept at the top of the repository; the code is `whiten.report`."""
