"""Output layer: atomic writers and table readers (`io`), figures (`plots`), geodesy (`geo`)."""
