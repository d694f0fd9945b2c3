color f()
{
    if (S > 0 & T > 0)
        return color(1);
    return color(0);
}
