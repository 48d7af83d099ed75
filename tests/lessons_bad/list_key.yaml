# Regression: TypeError: a list as a mapping key
{[1, 2]: a, [1, 2]: b}
