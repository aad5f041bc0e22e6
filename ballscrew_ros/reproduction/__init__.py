"""The reproduction report's pipeline: its jobs and their costs (:mod:`.jobs`), the work of one job with its
retries (:mod:`.work`), the checks of a recorded run against the offline loop (:mod:`.checks`), and the driver
that spreads the jobs over worker processes and draws figures as their runs come in (:mod:`.driver`)."""
