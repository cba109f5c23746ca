"""Paper figures beyond `pidexp.plots`' own, registered into `pidexp.plots.FIGURES`."""
