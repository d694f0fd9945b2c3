color f()
{
    color c = color(1);
    if (S > 0.5) { c = color(0) }
    return c;
}
