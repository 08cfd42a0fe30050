"""Run I/O: what watches and steers a run from outside the step (the MCAP recorder, pacing to
the clock, live clients' requests and tuning, the verdict) and runs saved to a file and
continued. Observers of the core: the core never imports them."""
