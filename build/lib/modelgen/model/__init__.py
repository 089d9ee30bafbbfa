"""What a user declares: variables, expressions, constraint families and objectives."""
