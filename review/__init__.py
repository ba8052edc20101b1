"""`drivelake review`: a local web app to review marks on a map and annotate visits into truth."""
