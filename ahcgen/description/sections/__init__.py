"""One reader per section of robot.yaml, each with its own keys and checks (docs/architecture.md,
"Where input is checked").  Each takes the raw value of its section, and what the sections
read before it produced, as explicit arguments, and returns frozen values;
``ahcgen.description.load`` calls them in document order."""
