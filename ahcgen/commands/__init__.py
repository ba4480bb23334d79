"""Click commands other than build, one module each; ahcgen.cli registers them.
Each module keeps heavy imports inside its command function so `ahcgen --help` stays fast."""
