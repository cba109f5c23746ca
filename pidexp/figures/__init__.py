"""Paper figures beyond `pidexp.figures.panels`' own, registered into `pidexp.figures.panels.FIGURES`."""
