color f()
{
    @
    return color(1);
}
