"""The calibration station in the browser (`dotcal ui`): camera.py runs each camera's port
on a thread of its own; server.py serves the page (static/) and carries states and
previews to it over a websocket."""
