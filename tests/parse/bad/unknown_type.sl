colour f()
{
    return color(1);
}
