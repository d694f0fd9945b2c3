// A shader with a syntax error on line 4.
color syntax_error()
{
    return color(0.5) * * max(dot(N, L), 0);
}
