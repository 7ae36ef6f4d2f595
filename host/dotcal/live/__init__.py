"""Live work with a camera: still-view capture, operator guidance, the progress display, and the
engines that calibrate or verify one or several cameras over their links."""
