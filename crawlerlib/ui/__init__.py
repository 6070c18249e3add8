"""ipywidgets apps for the lessons; they call the pure functions of the library and draw SVG."""
