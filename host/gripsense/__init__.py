"""gripsense: vision-guided pick and place with slip-compensating grip for the UFactory Lite 6."""

__version__ = "0.1.0"
