"""The operator's live view in a browser: page state from the fleet's messages, and its web server."""
